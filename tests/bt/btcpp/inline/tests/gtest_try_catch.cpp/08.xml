    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <AlwaysSuccess/>
          </TryCatch>
       </BehaviorTree>
    </root>
