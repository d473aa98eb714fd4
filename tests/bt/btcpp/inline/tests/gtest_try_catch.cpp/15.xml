    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <TestA/>   <!-- single try child -->
            <TestB/>   <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
