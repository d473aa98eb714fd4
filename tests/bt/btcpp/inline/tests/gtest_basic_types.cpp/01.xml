    <root BTCPP_format="4">
       <BehaviorTree>
          <Sequence>
            <AlwaysSuccess/>
            <AlwaysFailure/>
          </Sequence>
       </BehaviorTree>
    </root>
